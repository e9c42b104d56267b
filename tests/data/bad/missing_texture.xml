<scene version="3.0.0">
    <shape type="rectangle">
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/no_such_texture.png"/>
            </texture>
        </bsdf>
    </shape>
</scene>
