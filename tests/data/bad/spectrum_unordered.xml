<scene version="3.0.0">
    <bsdf type="diffuse" id="red">
        <spectrum name="reflectance" value="400:0.04, 500:0.06, 450:0.29, 700:0.64"/>
    </bsdf>
</scene>
