<scene version="3.0.0">
    <shape type="rectangle">
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="../scenes/assets/checker.png"/>
                <string name="wrap_mode" value="wrap"/>
            </texture>
        </bsdf>
    </shape>
</scene>
